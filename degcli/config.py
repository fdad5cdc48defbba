"""Configuration: TOML files validated with pydantic, values with units, and the bridge to the core.

A config has three tables, ``[material]`` (with ``[material.breakdown]``), ``[geometry]``
and ``[cycle]``; ``configs/vhb4910.toml`` is the commented example. Every dimensional
value is a plain number in SI units or a string with units ("40 mm"). After
validation all values are SI floats.

Errors are :class:`ConfigError`, whose message is one line naming the file, the key
and what is wrong.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from .units import UnitError, parse_quantity

VACUUM_PERMITTIVITY_F_PER_M = 8.8541878128e-12
BUNDLED_CONFIG = "vhb4910.toml"


class ConfigError(Exception):
    """A configuration that cannot be used; ``str()`` is the one-line message for the user."""


def _si(dimension: str):
    def convert(value):
        if isinstance(value, list):
            return [convert(v) for v in value]
        try:
            return parse_quantity(value, dimension)
        except UnitError as exc:
            raise ValueError(str(exc)) from None

    return BeforeValidator(convert)


Length = Annotated[float, _si("length")]
Pressure = Annotated[float, _si("pressure")]
Voltage = Annotated[float, _si("voltage")]
Permittivity = Annotated[float, _si("permittivity")]
Density = Annotated[float, _si("density")]
Number = Annotated[float, _si("dimensionless")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BreakdownConfig(_Strict):
    """True breakdown field E_B(lam) as a polynomial in stretch, highest power first."""

    coefficients: list[float] = Field(min_length=1)
    unit: str = "V/m"
    stretch_range: tuple[float, float] = (1.0, math.inf)

    @model_validator(mode="after")
    def _check(self):
        lo, hi = self.stretch_range
        if not (0 < lo < hi):
            raise ValueError(f"stretch_range: need 0 < low < high, got [{lo}, {hi}]")
        try:
            parse_quantity(f"1 {self.unit}", "electric field")
        except UnitError:
            raise ValueError(f"unit: {self.unit!r} is not a unit of electric field") from None
        return self

    @property
    def scale_to_V_per_m(self) -> float:
        return 1.0 if self.unit.strip() == "V/m" else parse_quantity(f"1 {self.unit}", "electric field")


MODEL_NAMES = ("ogden", "neo_hookean", "mooney_rivlin", "yeoh", "gent")


class MaterialConfig(_Strict):
    """The film: hyperelastic model, permittivity, breakdown law, optional density and rupture stretch."""

    name: str = "unnamed material"
    source: str | None = None
    added: str | None = None
    model: Literal["ogden", "neo_hookean", "mooney_rivlin", "yeoh", "gent"]
    mu: Pressure | list[Pressure] | None = None
    alpha: list[Number] | None = None
    Jlim: Number | None = None
    C10: Pressure | None = None
    C01: Pressure | None = None
    C1: Pressure | None = None
    C2: Pressure | None = None
    C3: Pressure | None = None
    permittivity: Permittivity | None = None
    relative_permittivity: Number | None = None
    density: Density | None = None
    rupture_stretch: Number | None = None
    breakdown: BreakdownConfig

    @model_validator(mode="after")
    def _check(self):
        from .core.materials import MODELS

        spec = MODELS[self.model]
        given = [p for p in MODEL_PARAMETERS if getattr(self, p) is not None]
        for p in given:
            if p not in spec.parameters:
                raise ValueError(f"{p}: not a parameter of the {self.model} model "
                                 f"(it takes {', '.join(spec.parameters)})")
        for p in spec.parameters:
            if getattr(self, p) is None:
                kind = "lists " if spec.term_parameters else ""
                raise ValueError(f"{p}: missing (the {self.model} model needs {kind}{' and '.join(spec.parameters)})")
        if self.model == "ogden":
            mu = self.mu_list
            if len(mu) != len(self.alpha) or not mu:
                raise ValueError(f"mu/alpha: lists of unequal length ({len(mu)} and {len(self.alpha)})")
            for k, (m, a) in enumerate(zip(mu, self.alpha)):
                if a == 0 or m * a <= 0:
                    raise ValueError(f"mu.{k}/alpha.{k}: each Ogden term needs mu*alpha > 0 "
                                     f"(got mu={m:g} Pa, alpha={a:g})")
        elif self.model in ("neo_hookean", "gent"):
            if len(self.mu_list) != 1:
                raise ValueError(f"mu: the {self.model} model takes one shear modulus, got {len(self.mu_list)}")
            if self.mu_list[0] <= 0:
                raise ValueError(f"mu: must be positive, got {self.mu_list[0]:g} Pa")
            if self.model == "gent" and self.Jlim <= 0:
                raise ValueError(f"Jlim: must be positive, got {self.Jlim:g}")
        elif self.model == "mooney_rivlin":
            if self.C10 + self.C01 <= 0:
                raise ValueError(f"C10/C01: the shear modulus 2 (C10 + C01) must be positive, got "
                                 f"{2 * (self.C10 + self.C01):g} Pa")
        elif self.model == "yeoh" and self.C1 <= 0:
            raise ValueError(f"C1: must be positive (the shear modulus is 2 C1), got {self.C1:g} Pa")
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
        return self

    @property
    def mu_list(self) -> list[float]:
        if self.mu is None:
            return []
        return self.mu if isinstance(self.mu, list) else [self.mu]

    @property
    def permittivity_F_per_m(self) -> float:
        if self.permittivity is not None:
            return self.permittivity
        return self.relative_permittivity * VACUUM_PERMITTIVITY_F_PER_M

    def hyperelastic_parameters(self) -> dict[str, float | list[float]]:
        """The model's parameters (SI): lists for term parameters, floats otherwise."""
        from .core.materials import MODELS

        spec = MODELS[self.model]
        out = {}
        for p in spec.parameters:
            v = self.mu_list if p == "mu" else getattr(self, p)
            out[p] = list(v) if p in spec.term_parameters else (v[0] if isinstance(v, list) else v)
        return out


MODEL_PARAMETERS = ("mu", "alpha", "Jlim", "C10", "C01", "C1", "C2", "C3")


class GeometryConfig(_Strict):
    """Reference size of the square film [m]."""

    L1: Length
    L2: Length
    L3: Length

    @model_validator(mode="after")
    def _check(self):
        for key in ("L1", "L2", "L3"):
            if getattr(self, key) <= 0:
                raise ValueError(f"{key}: must be positive, got {getattr(self, key):g} m")
        return self


class CycleConfig(_Strict):
    """The seed's cycle: stretch to lambda_m, prime at phi_in, relax; optional phi_out."""

    lambda_m: Number
    lambda_min: Number = 1.0
    phi_in: Voltage
    phi_out: Voltage | None = None
    breakdown_safety: Number = 1.0
    min_stress: Pressure = 0.0
    mechanical_control: Literal["stretch", "force"] = "stretch"

    @model_validator(mode="after")
    def _check(self):
        if self.lambda_min <= 0:
            raise ValueError(f"lambda_min: must be positive, got {self.lambda_min:g}")
        if self.lambda_m <= self.lambda_min:
            raise ValueError(f"lambda_m: must exceed lambda_min ({self.lambda_min:g}), got {self.lambda_m:g}")
        if self.phi_in <= 0:
            raise ValueError(f"phi_in: must be positive, got {self.phi_in:g} V")
        if self.phi_out is not None and self.phi_out <= self.phi_in:
            raise ValueError(f"phi_out: must exceed phi_in ({self.phi_in:g} V), got {self.phi_out:g} V")
        if self.breakdown_safety < 1:
            raise ValueError(f"breakdown_safety: must be at least 1, got {self.breakdown_safety:g}")
        return self


class DegConfig(_Strict):
    """A whole configuration."""

    material: MaterialConfig
    geometry: GeometryConfig
    cycle: CycleConfig

    @model_validator(mode="after")
    def _check_cross(self):
        check_design_domain(self)
        return self


def check_design_domain(cfg: DegConfig) -> None:
    """Raise ValueError (key: message) when the breakdown field is not positive over the stretches
    the cycle visits, the film's stress is not positive when stretched, or a Gent film would lock
    before lambda_m."""
    lo, hi = cfg.cycle.lambda_min, cfg.cycle.lambda_m
    lam = np.linspace(lo, hi, 512)
    eb = np.polyval(np.asarray(cfg.material.breakdown.coefficients, float), lam)
    bad = np.flatnonzero(eb <= 0)
    if bad.size:
        raise ValueError(
            f"material.breakdown.coefficients: the breakdown field is not positive at stretch "
            f"{lam[bad[0]]:.4g}, inside the stretches the cycle visits [{lo:g}, {hi:g}]")
    from .core.materials import Hyperelastic

    taut = lam[lam > 1.0]
    if taut.size:
        mat = Hyperelastic(cfg.material.model, cfg.material.hyperelastic_parameters())
        with np.errstate(all="ignore"):
            s = mat.stress(taut)
        bad = np.flatnonzero(~(s > 0))
        if bad.size and cfg.material.model != "gent":
            raise ValueError(f"material: the {cfg.material.model} model's equal-biaxial stress is not positive at "
                             f"stretch {taut[bad[0]]:.4g} (a stretched film must pull back); check its parameters")
    if cfg.material.model == "gent":
        from .core.materials import gent_locking_stretch

        lock = float(gent_locking_stretch(cfg.material.Jlim))
        if hi >= lock:
            raise ValueError(f"cycle.lambda_m: the Gent film locks at stretch {lock:.4g} (Jlim="
                             f"{cfg.material.Jlim:g}); lambda_m={hi:g} is beyond it")


# --- loading and error messages -------------------------------------------------------


def _known_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names valid at location loc (all but the last element) of the config tree."""
    current = model
    for part in loc[:-1]:
        field = current.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return []
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            current = ann
        else:
            return []
    return list(current.model_fields)


def _describe(error: dict) -> str:
    loc = tuple(error["loc"])
    key = ".".join(str(p) for p in loc) if loc else "(top level)"
    kind = error["type"]
    if kind == "extra_forbidden":
        known = _known_keys(DegConfig, loc)
        close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]}?)" if close else (f" (valid keys: {', '.join(known)})" if known else "")
        return f"{key}: unknown key{hint}"
    if kind == "missing":
        return f"{key}: missing"
    if kind == "literal_error":
        expected = error.get("ctx", {}).get("expected", "")
        return f"{key}: {error['input']!r} is not one of {expected}"
    msg = error["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
        # model-level checks name their own key, relative to the table they validate
        if loc and msg.split(" ")[0].endswith(":"):
            return f"{key}.{msg}" if key != "(top level)" else msg
        if not loc:
            return msg
    if kind in ("float_parsing", "float_type", "list_type", "string_type", "tuple_type", "too_short",
                "int_type", "bool_type", "model_type", "dict_type"):
        return f"{key}: {msg.lower()}, got {error['input']!r}"
    return f"{key}: {msg}"


def _describe_all(exc: ValidationError) -> str:
    # An unknown key first: a misspelt key also makes its correct name "missing".
    errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    # Union types (e.g. mu: number or list) report one error per branch: keep the most telling one.
    seen, lines = set(), []
    for e in errors:
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and ("[" in p or p in ("list", "float"))))
        e = dict(e, loc=loc)
        if loc in seen:
            continue
        seen.add(loc)
        lines.append(_describe(e))
    more = f" (and {len(lines) - 1} more problem{'s' if len(lines) > 2 else ''})" if len(lines) > 1 else ""
    return lines[0] + more


def parse_config(data: dict, source: str = "<config>") -> DegConfig:
    """Validate a config dict (a material preset expanded); raise ConfigError with one line
    ``source: key: problem``."""
    from .presets import apply_preset

    data = apply_preset(data, source)
    try:
        return DegConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {_describe_all(exc)}") from None


def load_config(path: str | Path | None = None) -> tuple[DegConfig, str]:
    """Read and validate a TOML config; no path: the bundled seed config.

    Returns the config and its name (the file's stem).
    """
    if path is None:
        text = resources.files("degcli.data").joinpath(BUNDLED_CONFIG).read_text(encoding="utf-8")
        source, name = f"(bundled) {BUNDLED_CONFIG}", Path(BUNDLED_CONFIG).stem
    else:
        p = Path(path)
        source, name = str(p), p.stem
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"{source}: no such file") from None
        except IsADirectoryError:
            raise ConfigError(f"{source}: is a directory, not a config file") from None
        except UnicodeDecodeError:
            raise ConfigError(f"{source}: not a text file (TOML must be UTF-8)") from None
        except OSError as exc:
            raise ConfigError(f"{source}: cannot read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML: {exc}") from None
    return parse_config(data, source), name


# --- bridge to the core -----------------------------------------------------------------


def build_design(cfg: DegConfig, n: int = 1, overrides: dict | None = None):
    """Core objects for a batch of n designs: (Membrane, CycleSpec).

    overrides maps parameter paths (see :data:`PARAMETER_PATHS`) to arrays of shape (n,) in SI
    units (breakdown coefficients in the config's unit), replacing the config's values.
    """
    from .core.breakdown import BreakdownFit
    from .core.cycle import CycleSpec
    from .core.materials import Hyperelastic
    from .core.membrane import Membrane

    values = design_values(cfg)
    for key, val in (overrides or {}).items():
        if key not in values:
            raise KeyError(key)
        values[key] = val

    def col(key):
        return np.broadcast_to(np.asarray(values[key], float), (n,)).copy()

    m = cfg.material
    from .core.materials import MODELS

    spec_m = MODELS[m.model]
    params = {}
    for p, v in m.hyperelastic_parameters().items():
        if p in spec_m.term_parameters:
            params[p] = np.stack([col(f"material.{p}.{k}") for k in range(len(v))], axis=-1)
        else:
            params[p] = col(parameter_path(p))
    P = len(m.breakdown.coefficients)
    coeffs = np.stack([col(f"material.breakdown.coefficients.{k}") for k in range(P)], axis=-1)
    membrane = Membrane(
        material=Hyperelastic(m.model, params),
        permittivity_F_per_m=col("material.permittivity"),
        breakdown=BreakdownFit(coeffs * m.breakdown.scale_to_V_per_m, tuple(m.breakdown.stretch_range)),
        L1_m=col("geometry.L1"), L2_m=col("geometry.L2"), L3_m=col("geometry.L3"),
        density_kg_per_m3=col("material.density"), rupture_stretch=col("material.rupture_stretch"),
    )
    spec = CycleSpec(
        lambda_m=col("cycle.lambda_m"), phi_in_V=col("cycle.phi_in"), lambda_min=col("cycle.lambda_min"),
        phi_out_V=col("cycle.phi_out"), breakdown_safety=col("cycle.breakdown_safety"),
        min_stress_Pa=col("cycle.min_stress"),
    )
    return membrane, spec


def parameter_path(name: str) -> str:
    """The dotted path of a scalar model parameter (mu keeps its list form, material.mu.0)."""
    return "material.mu.0" if name == "mu" else f"material.{name}"


def design_values(cfg: DegConfig) -> dict[str, float]:
    """Every numeric parameter of a config by its dotted path, in SI (nan: unset, inf: no rupture)."""
    m, g, c = cfg.material, cfg.geometry, cfg.cycle
    out: dict[str, float] = {}
    for p, v in m.hyperelastic_parameters().items():
        if isinstance(v, list):
            for k, x in enumerate(v):
                out[f"material.{p}.{k}"] = x
        else:
            out[parameter_path(p)] = v
    out["material.permittivity"] = m.permittivity_F_per_m
    out["material.density"] = math.nan if m.density is None else m.density
    out["material.rupture_stretch"] = math.inf if m.rupture_stretch is None else m.rupture_stretch
    for k, v in enumerate(m.breakdown.coefficients):
        out[f"material.breakdown.coefficients.{k}"] = v
    out.update({"geometry.L1": g.L1, "geometry.L2": g.L2, "geometry.L3": g.L3})
    out.update({
        "cycle.lambda_m": c.lambda_m, "cycle.lambda_min": c.lambda_min, "cycle.phi_in": c.phi_in,
        "cycle.phi_out": math.nan if c.phi_out is None else c.phi_out,
        "cycle.breakdown_safety": c.breakdown_safety, "cycle.min_stress": c.min_stress,
    })
    return out
