"""The config schema: one pydantic model per table, with the bridge to the registries (models, shapes,
loading modes) that the tables' keys and choices come from."""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from ..units import UnitError, parse_quantity, range_problem
from .domain import check_design_domain, check_geometry, check_timing
from .fields import (MAX_BRANCHES, STRETCH_RANGE, VACUUM_PERMITTIVITY_F_PER_M, Conductivity, Density, Dim,
                     ElectricField, Fraction, Length, Pressure, SafetyFactor, Stretch, Strict, Time, Voltage,
                     quantity, short, si_validator)


#: values said two ways, each parameter read in one (SI) form
PermittivityValue = quantity("permittivity", read="permittivity_F_per_m")
FrequencyValue = quantity("frequency", read="frequency_Hz")
PeriodValue = quantity("time", read="period_s")
#: the clamped lambda2 of a pure-shear strip: its parameter alone (1 when not given)
ClampedStretch = quantity("dimensionless", valid=STRETCH_RANGE, unset=1.0, loading="pure_shear")


def model_names() -> tuple[str, ...]:
    """The registered hyperelastic models."""
    from ..core.materials import MODELS

    return tuple(MODELS)


def parameter_names() -> set[str]:
    """Every parameter name of every registered model (keys of [material] that a model reads)."""
    from ..core.materials import MODELS

    return {p.name for m in MODELS.values() for p in m.parameters}


def _model_parameters(model: str, given: dict) -> dict:
    """The model's parameters from the [material] keys, in SI: lists for term parameters."""
    from ..core.materials import MODELS

    spec = MODELS[model]
    for key in given:
        if key not in spec.names:
            raise ValueError(f"{key}: not a parameter of the {model} model (it takes {', '.join(spec.names)})")
    out = {}
    for p in spec.parameters:
        if p.name not in given:
            kind = "lists " if spec.has_terms else ""
            raise ValueError(f"{p.name}: missing (the {model} model needs {kind}{' and '.join(spec.names)})")
        raw = given[p.name]
        values = raw if isinstance(raw, list) else [raw]
        if not p.per_term and len(values) != 1:
            raise ValueError(f"{p.name}: the {model} model takes one value, got a list of {len(values)}")
        si = []
        for k, v in enumerate(values):
            key = f"{p.name}.{k}" if isinstance(raw, list) else p.name
            if isinstance(v, (list, dict)):
                raise ValueError(f"{key}: expected a number or a value with units, got {short(v)}")
            try:
                x = parse_quantity(v, p.dimension)
            except UnitError as exc:
                raise ValueError(f"{key}: {exc}") from None
            problem = range_problem(x, p.dimension, p.valid)
            if problem:
                raise ValueError(f"{key}: {problem}")
            si.append(x)
        out[p.name] = si if p.per_term else si[0]
    problem = spec.validate(out)
    if problem:
        raise ValueError(problem)
    return out


class BreakdownConfig(Strict):
    """True breakdown field E_B(lam) as a polynomial in stretch, highest power first."""

    #: a parameter each, in the config's breakdown unit
    coefficients: Annotated[list[float], Dim("dimensionless")] = Field(min_length=1)
    unit: str = "V/m"
    stretch_range: tuple[float, float] = (1.0, math.inf)
    #: E_B(lam) times this: the film's strength relative to the fit (breakdown is Weibull-distributed;
    #: ``[[uncertainty]]`` draws it)
    factor: Annotated[float, Dim("dimensionless", valid=(1e-3, 1e3)), si_validator("dimensionless", (1e-3, 1e3))] = 1.0

    @model_validator(mode="after")
    def _check(self):
        lo, hi = self.stretch_range
        if not (0 < lo < hi):
            raise ValueError(f"stretch_range: need 0 < low < high, got [{lo}, {hi}]")
        for k, c in enumerate(self.coefficients):
            if not math.isfinite(c):
                raise ValueError(f"coefficients.{k}: {c!r} is not a finite number")
            if abs(c) > 1e30:
                raise ValueError(f"coefficients.{k}: {c:g} is outside the valid range (magnitude up to 1e+30)")
        if not self.unit.strip():
            raise ValueError("unit: empty; give the unit of the coefficients, e.g. \"MV/m\"")
        try:
            parse_quantity(f"1 {self.unit}", "electric field")
        except UnitError:
            raise ValueError(f"unit: {short(self.unit)} is not a unit of electric field") from None
        return self

    @property
    def scale_to_V_per_m(self) -> float:
        return 1.0 if self.unit.strip() == "V/m" else parse_quantity(f"1 {self.unit}", "electric field")


def _as_list(value):
    return value if isinstance(value, list) else [value]


class ViscoelasticConfig(Strict):
    """Viscoelastic branches (MODEL.md section 7): branch i is a neo-Hookean spring of shear modulus
    ``shear_moduli[i]`` in series with a dashpot of relaxation time ``relaxation_times[i]``, in
    parallel with the film's hyperelastic model (the equilibrium spring)."""

    shear_moduli: Annotated[list[Pressure], BeforeValidator(_as_list)] = Field(min_length=1)
    relaxation_times: Annotated[list[Time], BeforeValidator(_as_list)] = Field(min_length=1)
    #: where the values come from (a preset says)
    source: str | None = None

    @model_validator(mode="after")
    def _check(self):
        G, tau = self.shear_moduli, self.relaxation_times
        if len(G) != len(tau):
            raise ValueError(f"relaxation_times: {len(tau)} given for {len(G)} shear_moduli; give one per branch")
        if len(G) > MAX_BRANCHES:
            raise ValueError(f"shear_moduli: at most {MAX_BRANCHES} branches, got {len(G)}")
        for k, g in enumerate(G):
            if g < 0:
                raise ValueError(f"shear_moduli.{k}: must not be negative, got {g:g} Pa")
        for k, t in enumerate(tau):
            if t <= 0:
                raise ValueError(f"relaxation_times.{k}: must be positive, got {t:g} s")
        return self


class LeakageConfig(Strict):
    """Leakage through the film (Foo et al. 2012): conductivity sigma(E) = sigma_0 exp(|E| / field_scale)
    at the true field E."""

    sigma_0: Conductivity
    field_scale: ElectricField
    source: str | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.sigma_0 < 0:
            raise ValueError(f"sigma_0: must not be negative, got {self.sigma_0:g} S/m")
        if self.field_scale <= 0:
            raise ValueError(f"field_scale: must be positive, got {self.field_scale:g} V/m")
        return self


class MaterialConfig(Strict):
    """The film: hyperelastic model, permittivity, breakdown law, optional density and rupture stretch.

    The model's parameters (``mu``, ``alpha``, ``C10``, ...) are declared by the model registry
    (``core.materials.MODELS``) and collected into ``parameters`` (SI; lists for term parameters).
    """

    name: str = "unnamed material"
    source: str | None = None
    added: str | None = None
    model: str
    parameters: dict[str, float | list[float]] = Field(default_factory=dict)
    permittivity: PermittivityValue | None = None
    relative_permittivity: Annotated[float, Dim("dimensionless", parameter=False, valid=(1.0, 1e5)),
                                     si_validator("dimensionless", (1.0, 1e5))] | None = None
    density: Density | None = None
    rupture_stretch: Annotated[float, Dim("dimensionless", unset=math.inf, valid=STRETCH_RANGE),
                               si_validator("dimensionless", STRETCH_RANGE)] | None = None
    breakdown: BreakdownConfig
    viscoelastic: ViscoelasticConfig | None = None
    leakage: LeakageConfig | None = None
    #: what a fitted model was fitted on (``deg fit tensile --write`` records it): the load cases and the
    #: stretch range of the data; a cycle outside them is warned about
    fitted_load_cases: list[Literal["uniaxial", "biaxial", "planar"]] | None = None
    fitted_stretch_range: tuple[float, float] | None = None
    #: the covariance of each fit that wrote into this material (``[material.fit.tensile]``, ...): what a
    #: ``distribution = "fit"`` uncertainty draws from
    fit: dict[str, FitCovarianceConfig] | None = None

    @model_validator(mode="before")
    @classmethod
    def _collect_parameters(cls, data):
        if not isinstance(data, dict):
            return data
        if "parameters" in data:
            raise ValueError("parameters: unknown key (give the model's parameters directly, e.g. mu = ...)")
        names = parameter_names()
        given = {k: v for k, v in data.items() if k in names}
        rest = {k: v for k, v in data.items() if k not in names}
        model = data.get("model")
        if model is None:
            return rest  # "model: missing" follows
        if model not in model_names():
            expected = ", ".join(repr(m) for m in model_names())
            raise ValueError(f"model: {short(model)} is not one of {expected}")
        return {**rest, "parameters": _model_parameters(model, given)}

    @model_validator(mode="after")
    def _check(self):
        if (self.permittivity is None) == (self.relative_permittivity is None):
            raise ValueError("permittivity: give exactly one of permittivity or relative_permittivity")
        if self.permittivity is not None and self.permittivity <= 0:
            raise ValueError(f"permittivity: must be positive, got {self.permittivity:g} F/m")
        if self.relative_permittivity is not None and self.relative_permittivity <= 0:
            raise ValueError(f"relative_permittivity: must be positive, got {self.relative_permittivity:g}")
        if self.density is not None and self.density <= 0:
            raise ValueError(f"density: must be positive, got {self.density:g} kg/m^3")
        if self.rupture_stretch is not None and self.rupture_stretch <= 1:
            raise ValueError(f"rupture_stretch: must exceed 1, got {self.rupture_stretch:g}")
        if self.fitted_stretch_range is not None:
            lo, hi = self.fitted_stretch_range
            if not (0 < lo < hi < 1e3):
                raise ValueError(f"fitted_stretch_range: need 0 < low < high, got [{lo:g}, {hi:g}]")
        return self

    @property
    def permittivity_F_per_m(self) -> float:
        if self.permittivity is not None:
            return self.permittivity
        return self.relative_permittivity * VACUUM_PERMITTIVITY_F_PER_M


SheetLength = quantity("length", kinds=("sheet",))
Radius = quantity("length", kinds=("balloon", "diaphragm"))
Prestretch = quantity("dimensionless", valid=STRETCH_RANGE, unset=1.0, kinds=("diaphragm",))
#: a balloon's or a diaphragm's cycle may be given by the uncharged film's pressures instead of its stretches
HeldPressure = quantity("pressure", kinds=("balloon", "diaphragm"), when_given=True)


class GeometryConfig(Strict):
    """The film's reference geometry [m]: a sheet of L1 x L2 (``kind = "sheet"``, the default); a balloon of
    reference radius ``radius``; a diaphragm prestretched by ``prestretch`` to a frame of radius ``radius``.
    L3 is the thickness."""

    kind: str = "sheet"
    L1: SheetLength | None = None
    L2: SheetLength | None = None
    L3: Length
    radius: Radius | None = None
    prestretch: Prestretch | None = None

    @model_validator(mode="after")
    def _check(self):
        kinds = geometry_kinds()
        if self.kind not in kinds:
            close = difflib.get_close_matches(str(self.kind), kinds, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"kind: {short(self.kind)} is not one of {', '.join(map(repr, kinds))}{hint}")
        sheet = self.kind == "sheet"
        for key in ("L1", "L2"):
            if sheet and getattr(self, key) is None:
                raise ValueError(f"{key}: missing (a sheet has a length L1 and a width L2)")
            if not sheet and getattr(self, key) is not None:
                raise ValueError(f"{key}: a {self.kind} has no {key}; give its radius (and L3, its thickness)")
        if not sheet and self.radius is None:
            what = "reference radius R" if self.kind == "balloon" else "frame radius a"
            raise ValueError(f"radius: missing (a {self.kind} needs its {what})")
        if sheet and self.radius is not None:
            raise ValueError("radius: a sheet has no radius (kind = \"balloon\" or \"diaphragm\" has one)")
        if self.prestretch is not None and self.kind != "diaphragm":
            raise ValueError(f"prestretch: only a diaphragm has one (kind = \"diaphragm\"); this is a {self.kind}")
        for key in ("L1", "L2", "L3", "radius"):
            v = getattr(self, key)
            if v is not None and v <= 0:
                raise ValueError(f"{key}: must be positive, got {v:g} m")
        if self.prestretch is not None and self.prestretch < 1:
            raise ValueError(f"prestretch: must be at least 1 (the flat film is held stretched in its frame), "
                             f"got {self.prestretch:g}")
        return self

    @property
    def flat_stretch(self) -> float:
        """The least stretch of the geometry: a diaphragm's prestretch (flat), else 1."""
        return self.prestretch if self.prestretch is not None else 1.0


def geometry_kinds() -> tuple[str, ...]:
    """The geometries a film may have (``core.ports``): a sheet pulled at its edges, or driven by a pressure."""
    from ..core.ports import PORTS

    return tuple(PORTS)


def shape_names() -> tuple[str, ...]:
    from ..core.cycles import SHAPES

    return tuple(SHAPES)


def shape_inputs_unused(shape: str) -> frozenset[str]:
    """The [cycle] keys a registered shape does not read."""
    from ..core.cycles import SHAPES

    return SHAPES[shape].unused_inputs


class TimingConfig(Strict):
    """How fast the cycle runs: its frequency or period, the share of the period spent stretching
    (a -> b; the rest relaxes back), and the stretch against time on each leg."""

    frequency: FrequencyValue | None = None
    period: PeriodValue | None = None
    stretch_fraction: Fraction = 0.5
    profile: Literal["linear", "cosine"] = "linear"

    @model_validator(mode="after")
    def _check(self):
        if (self.frequency is None) == (self.period is None):
            raise ValueError("frequency: give exactly one of frequency or period")
        if self.frequency is not None and self.frequency <= 0:
            raise ValueError(f"frequency: must be positive, got {self.frequency:g} Hz")
        if self.period is not None and self.period <= 0:
            raise ValueError(f"period: must be positive, got {self.period:g} s")
        if not 0 < self.stretch_fraction < 1:
            raise ValueError(f"stretch_fraction: must lie between 0 and 1, got {self.stretch_fraction:g}")
        return self

    @property
    def frequency_Hz(self) -> float:
        return self.frequency if self.frequency is not None else 1.0 / self.period

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_Hz


def loading_names() -> tuple[str, ...]:
    from ..core.kinematics import LOADINGS

    return tuple(LOADINGS)


class CycleConfig(Strict):
    """The cycle: its shape (default: the seed's), stretch to lambda_m, prime at phi_in, relax; optional phi_out.
    loading: how the film is stretched (``core.kinematics``), with the clamped transverse stretch of a
    pure-shear strip."""

    shape: str = "seed"
    loading: str = "equibiaxial"
    transverse_stretch: ClampedStretch | None = None
    lambda_m: Stretch | None = None
    lambda_min: Stretch = 1.0
    #: a balloon or a diaphragm: the uncharged film's pressures at a and at b, instead of the stretches
    pressure_min: HeldPressure | None = None
    pressure_max: HeldPressure | None = None
    phi_in: Voltage | None = None
    phi_out: Voltage | None = None
    breakdown_safety: SafetyFactor = 1.0
    min_stress: Pressure = 0.0
    mechanical_control: Literal["stretch", "force", "pressure"] = "stretch"
    timing: TimingConfig | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.shape not in shape_names():
            raise ValueError(f"shape: {short(self.shape)} is not one of {', '.join(map(repr, shape_names()))}")
        if self.loading not in loading_names():
            close = difflib.get_close_matches(str(self.loading), loading_names(), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"loading: {short(self.loading)} is not one of "
                             f"{', '.join(map(repr, loading_names()))}{hint}")
        if self.transverse_stretch is not None:
            if self.loading != "pure_shear":
                raise ValueError(f"transverse_stretch: only a pure-shear strip has one (loading = \"pure_shear\"); "
                                 f"this film is loaded {self.loading}")
            if self.transverse_stretch < 1:
                raise ValueError(f"transverse_stretch: must be at least 1 (the clamped width is held stretched, "
                                 f"not compressed), got {self.transverse_stretch:g}")
        if self.phi_in is None and "phi_in" not in shape_inputs_unused(self.shape):
            raise ValueError(f"phi_in: missing (the {self.shape} cycle is primed at phi_in)")
        if self.lambda_min <= 0:
            raise ValueError(f"lambda_min: must be positive, got {self.lambda_min:g}")
        for stretch, held in (("lambda_m", "pressure_max"), ("lambda_min", "pressure_min")):
            if stretch in self.model_fields_set and getattr(self, held) is not None:
                raise ValueError(f"{held}: give {stretch} or {held}, not both (the pressure sets the stretch)")
            if getattr(self, held) is not None and getattr(self, held) < 0:
                raise ValueError(f"{held}: must be at least 0, got {getattr(self, held):g} Pa")
        if self.lambda_m is None and self.pressure_max is None:
            raise ValueError("lambda_m: missing (the stretch at b; a balloon or a diaphragm may give pressure_max)")
        if (self.pressure_min is not None and self.pressure_max is not None
                and self.pressure_max <= self.pressure_min):
            raise ValueError(f"pressure_max: must exceed pressure_min ({self.pressure_min:g} Pa), got "
                             f"{self.pressure_max:g} Pa")
        if self.lambda_m is not None and self.pressure_min is None and self.lambda_m <= self.lambda_min:
            raise ValueError(f"lambda_m: must exceed lambda_min ({self.lambda_min:g}), got {self.lambda_m:g}")
        if self.phi_in is not None and self.phi_in <= 0:
            raise ValueError(f"phi_in: must be positive, got {self.phi_in:g} V")
        if self.phi_out is not None and self.phi_out <= 0:
            raise ValueError(f"phi_out: must be positive, got {self.phi_out:g} V")
        unused = shape_inputs_unused(self.shape)
        if (self.phi_out is not None and self.phi_in is not None and self.phi_out <= self.phi_in
                and not unused & {"phi_in", "phi_out"}):
            raise ValueError(f"phi_out: must exceed phi_in ({self.phi_in:g} V), got {self.phi_out:g} V")
        if self.breakdown_safety < 1:
            raise ValueError(f"breakdown_safety: must be at least 1, got {self.breakdown_safety:g}")
        return self


#: distributions of an uncertain input and the keys each needs (``sd``: absolute with units, or relative "2 %")
DISTRIBUTIONS = {"normal": ("sd",), "lognormal": ("sd",), "uniform": ("low", "high"),
                 "triangular": ("low", "high"), "weibull": ("shape", "scale"), "fit": ()}


class FitCovarianceConfig(Strict):
    """The covariance of fitted parameters, as ``deg fit ... --write`` records it (``[material.fit.NAME]``):
    the parameters' dotted paths and their covariance, in the units the design reads them in (SI; a
    breakdown law's coefficients in its own unit)."""

    parameters: list[str] = Field(min_length=1)
    covariance: list[list[float]]

    @model_validator(mode="after")
    def _check(self):
        k = len(self.parameters)
        c = np.asarray(self.covariance, float) if all(len(r) == k for r in self.covariance) else None
        if c is None or c.shape != (k, k):
            raise ValueError(f"covariance: need {k} rows of {k} numbers (one per parameter)")
        if not np.all(np.isfinite(c)):
            raise ValueError("covariance: every entry must be a finite number")
        scale = np.sqrt(np.outer(np.abs(np.diag(c)), np.abs(np.diag(c)))) + 1e-300
        if np.any(np.abs(c - c.T) > 1e-6 * scale):
            raise ValueError("covariance: must be symmetric")
        if np.any(np.diag(c) < 0) or np.linalg.eigvalsh((c + c.T) / 2 / scale).min() < -1e-6:
            raise ValueError("covariance: must be positive semi-definite (a covariance)")
        return self


class UncertaintyConfig(Strict):
    """One uncertain input (``[[uncertainty]]``): a design parameter (dotted path or alias) and its
    distribution. Values are read in the parameter's own dimension by ``degcli.uncertainty`` (they need the design)."""

    parameter: str
    distribution: str
    sd: str | float | None = None
    low: str | float | None = None
    high: str | float | None = None
    shape: float | None = None
    scale: float | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.distribution not in DISTRIBUTIONS:
            close = difflib.get_close_matches(self.distribution, list(DISTRIBUTIONS), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"distribution: {short(self.distribution)} is not one of "
                             f"{', '.join(map(repr, DISTRIBUTIONS))}{hint}")
        needs = DISTRIBUTIONS[self.distribution]
        for key in needs:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: missing (a {self.distribution} distribution needs {' and '.join(needs)})")
        for key in ("sd", "low", "high", "shape", "scale"):
            if key not in needs and getattr(self, key) is not None:
                raise ValueError(f"{key}: a {self.distribution} distribution takes {' and '.join(needs)}, not {key}")
        for key in ("shape", "scale"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: must be a positive number, got {v!r}")
        return self


class DegConfig(Strict):
    """A whole configuration."""

    material: MaterialConfig
    geometry: GeometryConfig
    cycle: CycleConfig
    uncertainty: list[UncertaintyConfig] = Field(default_factory=list)

    @model_validator(mode="after")
    def _check_cross(self):
        check_geometry(self)
        check_design_domain(self)
        check_timing(self)
        return self
