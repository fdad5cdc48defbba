"""The four fits of ``deg fit`` as the public API: test data in (a CSV path or a pandas DataFrame), a
:class:`FitReport` out, with the fitted values, the TOML block deg reads and the command's JSON document.

    import degcli as deg
    report = deg.fit_tensile("configs/data/synthetic_vhb4910_uniaxial.csv", model="ogden")
    report.fit.parameters          # {'mu': [...], 'alpha': [...]}, SI
    print(report.toml)             # the [material] block
    report.write("design.toml")    # into a config, in place (comments kept, a .bak copy first)
    report.to_dict()               # equal to `deg fit tensile ... --json`

A DataFrame's columns are named as a CSV file's header cells (``stretch``, ``stress_kPa``,
``displacement_mm``). Errors are :class:`~degcli.errors.ConfigError` (bad data: one line naming the file,
the line and the column) or :class:`~degcli.errors.ParameterError` (a bad argument, by its name).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError, ParameterError

#: the most terms a fit takes (each more term multiplies the starts; published fits use up to 3 or 4)
MAX_TERMS = 6


@dataclass
class FitReport:
    """A fit and what deg makes of it.

    kind: "tensile", "viscoelastic", "breakdown" or "permittivity"; fit: the fit's own result (see
    ``degcli.fit``); document: its JSON document without the TOML and the figures; table, updates, remove,
    extra: the config block it writes (``[table]`` gets ``updates``, keys in ``remove`` go, each ``extra``
    (table, values) is a whole table of its own: a covariance); data: the data it was fitted to (SI arrays,
    for figures); written: (path, backup or None, created) once written into a config.
    """

    kind: str
    fit: object
    document: dict
    table: str
    updates: dict
    remove: tuple = ()
    extra: tuple = ()
    data: dict = field(default_factory=dict)
    sources: list = field(default_factory=list)
    written: tuple | None = None

    @property
    def warnings(self) -> list:
        return list(self.document.get("warnings", []))

    @property
    def parameter_units(self) -> dict:
        """A tensile fit's parameters and their SI units (from the model registry); empty for other fits."""
        if self.kind != "tensile":
            return {}
        from .core.materials import MODELS
        from .units import SI_UNITS

        model = MODELS[self.fit.model]
        return {name: SI_UNITS[model.parameter(name).dimension] for name in self.fit.parameters}

    @property
    def toml(self) -> str:
        """The TOML deg reads: the fitted block, then each whole table (a covariance for ``deg uq``)."""
        from .fit.toml_block import block_text

        text = block_text(self.table, self.updates)
        for name, values in self.extra:
            text += "\n" + block_text(name, values)
        return text

    def write(self, config) -> tuple[Path | None, bool]:
        """Put the fitted block into the config at ``config`` in place (a missing file is created from the
        bundled seed config): (the backup's path or None, created)."""
        from .fit.toml_block import write_into_config

        path = Path(config)
        try:
            backup, created = write_into_config(path, self.table, self.updates, self.remove, self.extra)
        except OSError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p('write')}: cannot write {path} ({exc.strerror or exc})") from None
        self.written = (path, backup, created)
        return backup, created

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg fit KIND --json`` (SI units)."""
        return {**self.document, "toml": self.toml, "figures": list(figures or [])}


def _report(kind, fit, document, table, updates, remove=(), extra=(), data=None, sources=(), write=None):
    from .fit.toml_block import block_problem

    problem = block_problem(table, updates, remove, extra)
    if problem:
        raise ConfigError(f"the fit's result is outside what deg accepts, so it is neither printed as TOML nor "
                          f"written: {problem}")
    report = FitReport(kind, fit, document, table, updates, tuple(remove), tuple(extra), dict(data or {}),
                       list(sources))
    if write is not None:
        report.write(write)
    return report


def _quantity(value, dim: str, parameter: str) -> float | None:
    """A positive quantity given as a number (SI) or a string with units, or None."""
    from .units import UnitError, parse_quantity, range_problem

    if value is None:
        return None
    try:
        v = parse_quantity(value, dim)
    except UnitError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: {exc}") from None
    if not v > 0:
        raise ParameterError(lambda p: f"{p(parameter)}: must be positive, got {value!r}")
    problem = range_problem(v, dim)
    if problem:
        raise ParameterError(lambda p: f"{p(parameter)}: {problem}")
    return v


def _name(source) -> str:
    return "the DataFrame" if hasattr(source, "to_csv") else str(source)


def load_case_entry(entry, default_case: str):
    """A load case of a joint fit: ``FILE``, ``"FILE:CASE"``, ``"FILE:CASE:WEIGHT"``, a DataFrame, or a tuple
    (source, case[, weight]) -> (source, case, weight)."""
    from .core.materials import LOAD_CASES

    if isinstance(entry, tuple):
        source, case, *rest = entry
        weight = float(rest[0]) if rest else 1.0
        if case not in LOAD_CASES:
            raise ConfigError(f"{_name(source)}: {case!r} is not a load case ({', '.join(LOAD_CASES)})")
        if not (weight > 0 and weight < 1e6):
            raise ConfigError(f"{_name(source)}: the weight must be a positive number, got {weight!r}")
        return source, case, weight
    if not isinstance(entry, (str, Path)):
        return entry, default_case, 1.0
    entry = str(entry)
    parts = entry.rsplit(":", 2)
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
        return Path(parts[0]), parts[1], 1.0
    if len(parts) == 2 and not Path(entry).exists() and parts[1] and "/" not in parts[1]:
        raise ConfigError(f"{entry}: {parts[1]!r} is not a load case ({', '.join(LOAD_CASES)})")
    return Path(entry), default_case, 1.0


def _column_scale(column, unit: str, dimension: str) -> float:
    """The factor to SI of a column read without a unit in its header, from the unit ``columns`` gives."""
    from .units import UnitError, parse_quantity

    if column.unit or not unit:
        return 1.0
    try:
        return parse_quantity(f"1 {unit}", dimension)
    except UnitError:
        raise ParameterError(lambda p: f"{p('columns')}: {unit!r} is not a unit of {dimension}") from None


def _force_columns(columns, gauge_length, width, thickness):
    """The force-displacement columns and the specimen: ((displacement, unit), (force, unit), L0, w, t)."""
    from .fit.data import split_header

    names = [c.strip() for c in columns.split(",")] if isinstance(columns, str) else [str(c) for c in columns]
    if len(names) != 2:
        raise ParameterError(lambda p: f"{p('columns')}: give two columns, displacement then force (got {columns!r})")
    specimen = (_quantity(gauge_length, "length", "gauge_length"), _quantity(width, "length", "width"),
                _quantity(thickness, "length", "thickness"))
    if None in specimen:
        raise ParameterError(lambda p: f"{p('columns')}: force-displacement data needs {p('gauge_length')}, "
                             f"{p('width')} and {p('thickness')}")
    return (split_header(names[0]), split_header(names[1])) + specimen


def _tensile_case(source, case, weight, force):
    """One load case's stretch and nominal stress [Pa] from its data (force-displacement: stress = F / (w t),
    stretch = 1 + u / L0)."""
    from .fit.data import read_columns
    from .fit.tensile import LoadCase

    if force is not None:
        (disp, disp_unit), (load, load_unit), L0, w, t = force
        cols, line_no = read_columns(source, {disp: "length", load: "force"})
        # a unit in `columns` holds for a header cell that gives none
        u = cols[disp].values * _column_scale(cols[disp], disp_unit, "length")
        F = cols[load].values * _column_scale(cols[load], load_unit, "force")
        stretch, stress = 1.0 + u / L0, F / (w * t)
    else:
        cols, line_no = read_columns(source, {"stretch": "dimensionless", "stress": "pressure"})
        stretch, stress = cols["stretch"].values, cols["stress"].values
    below = stretch < 1.0
    if below.any():
        k = int(below.argmax())
        raise ConfigError(f"{_name(source)}: line {line_no[k]}: stretch {stretch[k]:.6g} is below 1 (a {case} "
                          "tension test)")
    return LoadCase(case, stretch, stress, weight, _name(source))


def fit_tensile(data, model: str = "ogden", terms: int = 1, case: str = "uniaxial", relative: bool = False,
                columns=None, gauge_length=None, width=None, thickness=None, write=None) -> FitReport:
    """Fit a hyperelastic model to tensile tests (``deg fit tensile``): one load case, or several fitted
    together (one parameter set, each case weighted), by bounded least squares from several starts.

    data: a source or a list of them, each a CSV path or DataFrame (columns stretch, stress), a string
    ``"FILE:CASE[:WEIGHT]"`` or a tuple (source, case[, weight]); case: the load case of a source given
    without one (uniaxial, planar, biaxial). columns: force-displacement columns instead ("displacement_mm,
    force_N" or a pair), with the specimen's gauge_length, width and thickness (numbers in SI or strings
    with units). write: also put the block into this config."""
    from .core.materials import LOAD_CASES, MODELS
    from .fit.data import require_points, require_spread
    from .fit.tensile import fit_load_cases, parameter_count
    from .fit.toml_block import covariance_updates, hyperelastic_remove, material_updates, provenance_updates
    from .present.report import json_value

    if model not in MODELS:
        raise ParameterError(lambda p: f"{p('model')}: {model!r} is not one of {', '.join(MODELS)}")
    if case not in LOAD_CASES:
        raise ParameterError(lambda p: f"{p('case')}: {case!r} is not a load case ({', '.join(LOAD_CASES)})")
    if not 1 <= terms <= MAX_TERMS:
        raise ParameterError(lambda p: f"{p('terms')}: need 1 to {MAX_TERMS} terms, got {terms}")
    if terms != 1 and not MODELS[model].has_terms:
        raise ParameterError(lambda p: f"{p('terms')}: the {model} model has no terms (got {terms})")
    force = _force_columns(columns, gauge_length, width, thickness) if columns is not None else None
    entries = data if isinstance(data, list) else [data]
    cases = [_tensile_case(*load_case_entry(e, case), force) for e in entries]
    where = ", ".join(c.source for c in cases)
    require_points(where, sum(c.stretch.size for c in cases), parameter_count(model, terms), f"the {model} model")
    require_spread(where, np.concatenate([c.stretch for c in cases]), "stretch")
    fit = fit_load_cases(cases, model, terms, relative)

    updates = material_updates(fit.model, fit.parameters)
    updates.update(provenance_updates(fit))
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
    extra = ()
    if fit.covariance is not None:  # what a distribution = "fit" uncertainty draws from (deg uq)
        extra = (("material.fit.tensile",
                  covariance_updates([f"material.{n}" for n in fit.covariance_names], fit.covariance)),)
    return _report("tensile", fit, doc, "material", updates, hyperelastic_remove(fit.model), extra,
                   sources=[c.source for c in cases], write=write)


def _timing_problem(config) -> str | None:
    """Why branches cannot be written into the config at path (it has no [cycle.timing]), or None."""
    import tomllib

    path = Path(config)
    if not path.is_file():
        return None
    try:
        cycle = tomllib.loads(path.read_text(encoding="utf-8")).get("cycle", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None  # the writer says what is wrong with it, as for every block
    if isinstance(cycle, dict) and "timing" not in cycle:
        return (f"{path}: cycle.timing: missing; [material.viscoelastic] needs the cycle's timing ([cycle.timing] "
                "frequency = \"0.5 Hz\" or period = \"2 s\"): nothing fitted, nothing written")
    return None


def fit_viscoelastic(data, branches: int = 3, case: str = "uniaxial", config=None, write=None) -> FitReport:
    """Fit viscoelastic branches (moduli and relaxation times, with standard errors) to a relaxation or cyclic
    tensile test (``deg fit viscoelastic``; data: time, stretch and nominal stress columns), beside the
    hyperelastic model of ``config`` (a Design or a path; default the bundled seed's) as the equilibrium
    spring. write: also put the branches into this config (refused before the fit when it has no
    [cycle.timing])."""
    from .api import _as_design
    from .core.materials import LOAD_CASES, Hyperelastic
    from .fit.data import read_columns
    from .fit.toml_block import viscoelastic_updates
    from .fit.viscoelastic import fit_branches
    from .present.report import json_value

    if case not in LOAD_CASES:
        raise ParameterError(lambda p: f"{p('case')}: {case!r} is not a load case ({', '.join(LOAD_CASES)})")
    design = _as_design(config)
    m = design.config.material
    problem = None if write is None else _timing_problem(write)
    if problem:
        raise ParameterError(lambda p: f"{p('write')}: {problem}")
    cols, line_no = read_columns(data, {"time": "time", "stretch": "dimensionless", "stress": "pressure"})
    t, lam, s = cols["time"].values, cols["stretch"].values, cols["stress"].values
    bad = lam <= 0
    if bad.any():
        k = int(bad.argmax())
        raise ConfigError(f"{_name(data)}: line {line_no[k]}: stretch {lam[k]:.6g} is not positive")
    fit = fit_branches(t, lam, s, Hyperelastic(m.model, m.parameters), case, branches, source=_name(data))
    source = (f"fitted by deg fit viscoelastic to {Path(_name(data)).name} ({fit.case}, {fit.points} points, RMSE "
              f"{fit.rmse_Pa:.3g} Pa) beside the {m.model} model of {design.name}")
    doc = {"load_case": fit.case, "branches": len(fit.shear_moduli_Pa), "shear_moduli_Pa": fit.shear_moduli_Pa,
           "relaxation_times_s": fit.relaxation_times_s, "stderr": {"shear_moduli_Pa": fit.stderr_shear_moduli_Pa,
                                                                    "relaxation_times_s": fit.stderr_relaxation_times_s},
           "rmse_Pa": fit.rmse_Pa, "r2": json_value(fit.r2), "points": fit.points,
           "equilibrium": {"config": design.name, "model": m.model}, "seconds": fit.seconds, "warnings": fit.warnings}
    return _report("viscoelastic", fit, doc, "material.viscoelastic", viscoelastic_updates(fit, source),
                   data={"time_s": t, "stretch": lam, "stress_Pa": s}, sources=[_name(data)], write=write)


def fit_breakdown(data, degree: int = 3, write=None) -> FitReport:
    """Fit the true breakdown field as a polynomial in stretch (``deg fit breakdown``; data: stretch and field
    columns), with the AICc of every degree to compare. write: also put the law into this config."""
    from .fit.data import read_columns, require_points, require_spread
    from .fit.dielectric import fit_breakdown as fit_polynomial
    from .fit.toml_block import breakdown_updates, covariance_updates
    from .present.report import json_value

    if degree < 0:
        raise ParameterError(lambda p: f"{p('degree')}: must not be negative, got {degree}")
    cols, line_no = read_columns(data, {"stretch": "dimensionless", "field": "electric field"})
    require_points(_name(data), cols["stretch"].values.size, degree + 1, f"a degree-{degree} polynomial")
    if degree > 0:
        require_spread(_name(data), cols["stretch"].values, "stretch")
    lam, E = cols["stretch"].values, cols["field"].values
    for what, arr, unit in (("stretch", lam, ""), ("breakdown field", E, " V/m")):  # (a field is a magnitude)
        bad = arr <= 0
        if bad.any():
            k = int(bad.argmax())
            raise ConfigError(f"{_name(data)}: line {line_no[k]}: {what} {arr[k]:.6g}{unit} is not positive")
    fit = fit_polynomial(lam, E, degree)
    doc = {"model": "breakdown_polynomial",
           "parameters": {"coefficients": fit.coefficients_V_per_m, "stretch_range": list(fit.stretch_range)},
           "stderr": {"coefficients": fit.stderr_V_per_m}, "r2": json_value(fit.r2), "rmse_V_per_m": fit.rmse_V_per_m,
           "points": int(lam.size), "aicc": {str(k): v for k, v in fit.aicc.items()}, "best_degree": fit.best_degree,
           "warnings": fit.warnings}
    cov = covariance_updates([f"material.breakdown.coefficients.{k}" for k in range(degree + 1)],
                             np.asarray(fit.covariance) / 1e12)  # in MV/m, the unit the coefficients are written in
    return _report("breakdown", fit, doc, "material.breakdown", breakdown_updates(fit.coefficients_V_per_m,
                                                                                   fit.stretch_range),
                   extra=(("material.fit.breakdown", cov),), sources=[_name(data)], write=write)


def fit_permittivity(data, area, thickness, write=None) -> FitReport:
    """The permittivity from capacitance, C = eps lam^4 A0 / L3 (``deg fit permittivity``; data: a capacitance
    column, optionally a stretch column; lam = 1 without one). area: the electrode's (reference) area,
    thickness: the film's (reference) thickness (numbers in SI or strings with units). write: also put it
    into this config."""
    from .fit.data import read_columns, require_points
    from .fit.dielectric import fit_permittivity as fit_capacitance
    from .fit.toml_block import covariance_updates, permittivity_updates
    from .present.report import json_value

    A = _quantity(area, "area", "area")
    L3 = _quantity(thickness, "length", "thickness")
    if A is None or L3 is None:
        raise ParameterError(lambda p: f"{p('area')} and {p('thickness')}: both are needed")
    cols, line_no = read_columns(data, {"capacitance": "capacitance"}, optional={"stretch": "dimensionless"})
    require_points(_name(data), cols["capacitance"].values.size, 1, "the permittivity")
    C = cols["capacitance"].values
    lam = cols["stretch"].values if "stretch" in cols else None
    for arr, what in ((C, "capacitance"), (lam, "stretch")):
        if arr is not None and (arr <= 0).any():
            k = int((arr <= 0).argmax())
            raise ConfigError(f"{_name(data)}: line {line_no[k]}: {what} {arr[k]:.6g} is not positive")
    fit = fit_capacitance(C, A, L3, lam)
    warnings = []
    if fit.permittivity_F_per_m and fit.stderr_F_per_m / fit.permittivity_F_per_m > 0.5:
        warnings.append("the permittivity is poorly determined: standard error over 50% of its value")
    doc = {"model": "permittivity",
           "parameters": {"permittivity": fit.permittivity_F_per_m, "relative_permittivity": fit.relative_permittivity},
           "stderr": {"permittivity": fit.stderr_F_per_m, "relative_permittivity": fit.relative_stderr},
           "r2": json_value(fit.r2) if lam is not None else None, "rmse_F": fit.rmse_F, "points": int(C.size),
           "warnings": warnings}
    cov = covariance_updates(["material.permittivity"], [[fit.stderr_F_per_m**2]])
    return _report("permittivity", fit, doc, "material", permittivity_updates(fit.permittivity_F_per_m),
                   ("relative_permittivity",), (("material.fit.permittivity", cov),),
                   data={"stretch": lam}, sources=[_name(data)], write=write)
