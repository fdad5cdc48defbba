"""A design: a validated configuration (SI inside), its parameters by dotted path, and a validated edit.

    design = Design.load("configs/vhb4910.toml")      # or Design.load() for the bundled seed
    design.replace(phi_in="2 kV")                     # aliases or dotted paths, values with units
    design.replace(**{"material.C10": "8 kPa"})       # re-validated like the file itself
    design.replace(shape="envelope")                  # settings too: shape, mechanical_control
    membrane, spec = design.batch()                   # the core's objects, a batch of one

Every numeric value of a config is a *parameter* with a dotted path (``cycle.lambda_m``,
``geometry.L3``, ``material.mu.0``, ``material.breakdown.coefficients.3``), a dimension and an
SI unit. The table is derived: the model's parameters from the model registry
(``core.materials.MODELS``), the other values from the config schema's quantity markers.
Sweeps, ``replace`` and the optimiser all read it.
"""

from __future__ import annotations

import copy
import difflib
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from .config import (
    ConfigError,
    CycleConfig,
    DegConfig,
    GeometryConfig,
    MaterialConfig,
    field_dim,
    parse_config,
    read_config,
)
from .units import SI_UNITS


@dataclass(frozen=True)
class ParameterInfo:
    """A numeric design parameter: dotted path, dimension (units.SI_UNITS key), SI unit, value (SI; nan
    or inf where unset)."""

    path: str
    dimension: str
    unit: str
    value: float


#: Settings that are not numbers, which :meth:`Design.replace` also changes: name -> dotted path.
SETTINGS = {"shape": "cycle.shape", "mechanical_control": "cycle.mechanical_control", "loading": "cycle.loading"}


#: Keys that say the same thing: setting one removes the others.
_EXCLUSIVE = {"material.permittivity": ("relative_permittivity",),
              "material.relative_permittivity": ("permittivity",),
              "cycle.timing.frequency": ("period",),
              "cycle.timing.period": ("frequency",)}

#: Names that stand for a dotted path besides the leaf names (``deg sweep cycle.frequency``).
_EXTRA_ALIASES = {"cycle.frequency": "cycle.timing.frequency", "cycle.period": "cycle.timing.period"}


class Design:
    """One validated design. Build it with :meth:`load` or :meth:`from_dict`; edit it with :meth:`replace`."""

    def __init__(self, config: DegConfig, data: dict, name: str, source: str):
        self.config = config
        self._data = data  # the table as written (preset expanded): what replace edits
        self.name = name
        self.source = source
        self._parameters = None
        self._batches = {}  # n -> (Membrane, CycleSpec) without overrides: a design does not change

    # --- construction ---------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path | None = None) -> "Design":
        """Read and validate a TOML config; no path: the bundled seed config. Raises ConfigError."""
        data, name, source = read_config(path)
        return cls.from_dict(data, name, source)

    @classmethod
    def from_dict(cls, data: dict, name: str = "design", source: str = "<config>") -> "Design":
        """Validate a config table (as TOML gives it). Raises ConfigError."""
        from .presets import apply_preset

        data = apply_preset(data, source)
        return cls(parse_config(data, source), data, name, source)

    def replace(self, **changes) -> "Design":
        """A new design with values changed: keys are dotted paths or aliases, values numbers (SI) or
        strings with units. Re-validated; raises ConfigError (one line, like the config loader)."""
        data = copy.deepcopy(self._data)
        mode = changes.get("loading", changes.get("cycle.loading", self.loading))
        for key, value in changes.items():
            if key in SETTINGS or key in SETTINGS.values():
                path = SETTINGS.get(key, key)
            else:
                # a parameter of the loading mode the change sets (replace(loading="pure_shear", transverse_stretch=2))
                path = next((p for p, (m, _) in mode_parameters().items()
                             if m == mode and key in (p, p.rpartition(".")[2])), None) or self.resolve(key)
            _assign(data, path, value)
        what = ", ".join(f"{k} = {v}" for k, v in changes.items())
        return Design.from_dict(data, self.name, f"{self.source} (with {what})" if changes else self.source)

    # --- what it is -----------------------------------------------------------------
    @property
    def material_name(self) -> str:
        return self.config.material.name

    @property
    def model(self) -> str:
        return self.config.material.model

    @property
    def shape(self) -> str:
        return self.config.cycle.shape

    @property
    def loading(self) -> str:
        """The loading mode's name (``core.kinematics``)."""
        return self.config.cycle.loading

    @property
    def force_control(self) -> bool:
        """The driver imposes the load (a force, or a balloon's or diaphragm's pressure): instability fails
        a design."""
        return self.config.cycle.mechanical_control in ("force", "pressure")

    @property
    def geometry(self) -> str:
        """The geometry's kind (``core.ports``): "sheet", "balloon" or "diaphragm"."""
        return self.config.geometry.kind

    def warnings(self) -> list[str]:
        """What the config sets that its cycle shape does not use, one line each."""
        cyc, mat = self.config.cycle, self.config.material
        unused = self.shape_class.unused_inputs
        out = [f"cycle.{key}: set but not used by the {self.shape} cycle ({self.shape_class.description})"
               for key in sorted(unused) if getattr(cyc, key, None) is not None]
        from .core.kinematics import LOADINGS

        case = LOADINGS[self.loading].fit_case
        if mat.fitted_load_cases is not None and case not in mat.fitted_load_cases:
            out.append(f"material: the {mat.model} model was fitted on {' and '.join(mat.fitted_load_cases)} data "
                       f"only, and the cycle is {LOADINGS[self.loading].label}: a fit can be far off in another "
                       f"load case; fit {case} data too")
        if mat.fitted_stretch_range is not None:
            out += self._extrapolation_warnings()
        return out

    def _extrapolation_warnings(self) -> list[str]:
        """Whether the cycle takes the model beyond what its data showed it, compared as the model sees it:
        by the invariant I1 (a uniaxial 5 is I1 = 25.4, an equal-biaxial 4 is I1 = 32), not by the stretch."""
        import numpy as np

        from .core.kinematics import LOADINGS, loading
        from .core.materials import invariants, planar_invariants

        cyc, mat = self.config.cycle, self.config.material
        lo, hi = mat.fitted_stretch_range
        cases = mat.fitted_load_cases or ["uniaxial"]
        data_hi = max(float(invariants(hi, c)[0]) for c in cases)
        data_lo = min(float(invariants(lo, c)[0]) for c in cases)
        mode = loading(self.loading, cyc.transverse_stretch)
        l1 = np.linspace(cyc.lambda_min, cyc.lambda_m, 64)
        i1 = planar_invariants(l1, mode.uncharged_transverse(l1))[0][0]
        cyc_hi, cyc_lo = float(np.max(i1)), float(np.min(i1))
        where = f"{LOADINGS[self.loading].label} {cyc.lambda_min:g} to {cyc.lambda_m:g}"
        fitted = f"{' and '.join(cases)} stretches {lo:g} to {hi:g}"
        if cyc_hi > data_hi * (1 + 1e-9):
            return [f"material: the {mat.model} model was fitted on {fitted} (the invariant I1 up to "
                    f"{data_hi:.4g}); the cycle ({where}) takes it to I1 = {cyc_hi:.4g}, where the fit is "
                    "extrapolated"]
        if cyc_lo < data_lo * (1 - 1e-9) and data_lo > 3.5:  # data that start well away from small strain
            return [f"material: the {mat.model} model was fitted on {fitted} (I1 from {data_lo:.4g}); the cycle "
                    f"({where}) goes down to I1 = {cyc_lo:.4g}, where the fit is extrapolated"]
        return []

    @property
    def shape_class(self):
        """The registered cycle shape (a :class:`~degcli.core.cycles.CycleResult` subclass)."""
        from .core.cycles import SHAPES

        return SHAPES[self.shape]

    @property
    def runs_in_time(self) -> bool:
        """Whether the cycle runs in time: a [cycle.timing] and a film with viscoelastic branches or leakage
        (the core's rule, ``core.cycles.runs_in_time``)."""
        from .core.cycles import runs_in_time

        return runs_in_time(*self.batch())

    def check_used(self, path: str, parameter: str) -> None:
        """ConfigError when a parameter is one the design's cycle shape does not read (given as the call's
        ``parameter``)."""
        from .errors import ParameterError

        table, _, key = path.partition(".")
        if table == "cycle" and key in self.shape_class.unused_inputs:
            raise ParameterError(lambda p: f"{p(parameter)}: the {self.shape} cycle does not use {path} "
                                 f"({self.shape_class.description})")

    def __repr__(self) -> str:
        return f"Design({self.name!r}, {self.material_name}, {self.model}, shape={self.shape})"

    # --- parameters -------------------------------------------------------------------
    def parameters(self) -> dict[str, ParameterInfo]:
        """Every numeric parameter by dotted path: the model's from the model registry, every other from the
        config schema's quantity markers (:func:`schema_parameters`)."""
        if self._parameters is None:  # a design does not change (replace makes a new one)
            self._parameters = self._parameter_table()
        return dict(self._parameters)

    def _parameter_table(self) -> dict[str, ParameterInfo]:
        from .core.materials import MODELS

        cfg = self.config
        out: dict[str, ParameterInfo] = {}

        def put(path, dim, value):
            out[path] = ParameterInfo(path, dim, SI_UNITS[dim], float(value))

        for p in MODELS[cfg.material.model].parameters:
            v = cfg.material.parameters[p.name]
            if p.per_term:
                for k, x in enumerate(v):
                    put(f"material.{p.name}.{k}", p.dimension, x)
            else:
                put(f"material.{p.name}", p.dimension, v)
        for path, dimension, value in schema_parameters(cfg):
            put(path, dimension, value)
        return out

    def values(self) -> dict[str, float]:
        """Every numeric parameter's SI value by dotted path."""
        return {k: p.value for k, p in self.parameters().items()}

    def aliases(self) -> dict[str, str]:
        """Short names: a parameter's last name when no other shares it; a term parameter's name is its
        first term (``mu`` -> ``material.mu.0``)."""
        paths = list(self.parameters())
        leaf: dict[str, list[str]] = {}
        for path in paths:
            parts = path.split(".")
            name = parts[-2] if parts[-1].isdigit() else parts[-1]
            if parts[-1].isdigit() and parts[-1] != "0":
                continue
            leaf.setdefault(name, []).append(path)
        out = {name: ps[0] for name, ps in leaf.items() if len(ps) == 1 and name != "coefficients"}
        out.update({a: p for a, p in _EXTRA_ALIASES.items() if p in paths})
        return out

    def resolve(self, name: str) -> str:
        """The dotted path of a parameter name or alias; ConfigError naming the closest valid one."""
        paths = self.parameters()
        if name in paths:
            return name
        aliases = self.aliases()
        if name in aliases:
            return aliases[name]
        if name.endswith(".0") and name[:-2] in paths:  # a scalar parameter by its list form
            return name[:-2]
        for path, (mode, _) in mode_parameters().items():
            if name in (path, path.rpartition(".")[2]):
                raise ConfigError(f"{path}: only a {mode} film has it (cycle.loading = {mode!r}); this film is "
                                  f"loaded {self.loading}")
        close = difflib.get_close_matches(name, list(aliases) + list(paths), n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]}?)" if close else ""
        shown = ", ".join(list(aliases)[:8]) + (", ..." if len(aliases) > 8 else "")
        raise ConfigError(f"unknown parameter {name!r}{hint}; give a name ({shown}) or a dotted path "
                          "(cycle.lambda_m, material.mu.0)")

    # --- the core's objects -------------------------------------------------------------
    def _port(self, col):
        """The pressure port of a balloon or a diaphragm (``core.ports``) from the columns, or None for a sheet."""
        from .core.ports import port_for

        kind = self.config.geometry.kind
        if kind == "sheet":
            return None
        return port_for(kind, col("geometry.radius"), col("geometry.L3"),
                        col("geometry.prestretch") if kind == "diaphragm" else None)

    def batch(self, n: int = 1, overrides: dict | None = None):
        """(Membrane, CycleSpec) for n designs. overrides: dotted path -> array of shape (n,) in SI
        (breakdown coefficients in the config's unit); the others stay scalars. Without overrides, built once
        per n, their arrays read-only (the core does not write into its inputs)."""
        if not overrides and n in self._batches:
            return self._batches[n]
        from .core.breakdown import BreakdownFit
        from .core.cycles import CycleSpec
        from .core.kinematics import loading
        from .core.materials import MODELS, Hyperelastic
        from .core.membrane import Membrane
        from .core.viscoelastic import Branches, Leakage

        values = self.values()
        for key, val in (overrides or {}).items():
            if key not in values:
                raise KeyError(key)
            values[key] = val

        if (overrides and "geometry.prestretch" in overrides and "cycle.lambda_min" not in overrides
                and "lambda_min" not in self._data.get("cycle", {})):
            values["cycle.lambda_min"] = overrides["geometry.prestretch"]  # a diaphragm's cycle starts flat

        def col(key):
            return np.broadcast_to(np.asarray(values[key], float), (n,)).copy()

        def stack(key):  # a list parameter's elements, key.0, key.1, ...: (n, elements)
            return np.stack([col(f"{key}.{k}") for k in range(sum(1 for _ in _indexed(values, key)))], axis=-1)

        m = self.config.material
        params = {p.name: stack(f"material.{p.name}") if p.per_term else col(f"material.{p.name}")
                  for p in MODELS[m.model].parameters}
        coeffs = stack("material.breakdown.coefficients")
        port = self._port(col)
        # a balloon's or a diaphragm's film as the square sheet of its reference area: every energy is its
        side = (col("geometry.L1"), col("geometry.L2")) if port is None else (np.sqrt(port.reference_area_m2),) * 2
        membrane = Membrane(
            material=Hyperelastic(m.model, params),
            permittivity_F_per_m=col("material.permittivity"),
            breakdown=BreakdownFit(coeffs * (m.breakdown.scale_to_V_per_m * col("material.breakdown.factor"))[:, None],
                                   tuple(m.breakdown.stretch_range)),
            L1_m=side[0], L2_m=side[1], L3_m=col("geometry.L3"),
            density_kg_per_m3=col("material.density"), rupture_stretch=col("material.rupture_stretch"),
            loading=loading(self.loading, col("cycle.transverse_stretch") if "cycle.transverse_stretch" in values
                            else None),
        )
        if port is not None:
            membrane = replace(membrane, port=port)
        ve, lk, tm = m.viscoelastic, m.leakage, self.config.cycle.timing
        if ve is not None:
            branches = Branches(stack("material.viscoelastic.shear_moduli"),
                                stack("material.viscoelastic.relaxation_times"))
            membrane = replace(membrane, branches=branches)
        if lk is not None:
            membrane = replace(membrane, leakage=Leakage(col("material.leakage.sigma_0"),
                                                         col("material.leakage.field_scale")))
        timing = {}
        if tm is not None:
            f = col("cycle.timing.frequency")
            if overrides and "cycle.timing.period" in overrides:  # a swept period sets the frequency
                f = 1.0 / col("cycle.timing.period")
            timing = dict(frequency_Hz=f, stretch_fraction=col("cycle.timing.stretch_fraction"),
                          cosine_profile=tm.profile == "cosine")
        stretch = {"lambda_m": col("cycle.lambda_m"), "lambda_min": col("cycle.lambda_min")}
        if overrides and port is not None:  # a cycle given by its pressures: each design's own stretches
            from .core.ports import stretch_at_pressure

            for held, key in (("cycle.pressure_max", "lambda_m"), ("cycle.pressure_min", "lambda_min")):
                if held in values:
                    stretch[key] = stretch_at_pressure(port, membrane, col(held))[0]
        spec = CycleSpec(
            lambda_m=stretch["lambda_m"], phi_in_V=col("cycle.phi_in"), lambda_min=stretch["lambda_min"],
            phi_out_V=col("cycle.phi_out"), breakdown_safety=col("cycle.breakdown_safety"),
            min_stress_Pa=col("cycle.min_stress"), force_control=self.force_control, **timing,
        )
        if not overrides:  # (shared by every run of this design: read-only, so no caller changes another's)
            self._batches[n] = (_read_only(membrane), _read_only(spec))
        return membrane, spec


def _read_only(obj):
    """obj, every array it holds (in dataclass fields, dicts and tuples, at any depth) made read-only."""
    if isinstance(obj, np.ndarray):
        obj.flags.writeable = False
    elif isinstance(obj, dict):
        for v in obj.values():
            _read_only(v)
    elif isinstance(obj, (tuple, list)):
        for v in obj:
            _read_only(v)
    elif is_dataclass(obj) and not isinstance(obj, type):
        for f in fields(obj):
            _read_only(getattr(obj, f.name))
    return obj


def _indexed(values: dict, key: str):
    """The paths key.0, key.1, ... that values has, in order."""
    k = 0
    while f"{key}.{k}" in values:
        yield f"{key}.{k}"
        k += 1


def schema_parameters(cfg: DegConfig):
    """(dotted path, dimension, SI value) of every value the config schema marks as a design parameter
    (``config.fields.Dim``), table by table, each table's own values before its sub-tables': a list gives
    one per element, an unset value its ``unset``, a table not given none, and a loading mode's parameter
    is there in that mode alone."""
    tables = [(name, getattr(cfg, name)) for name in ("material", "geometry", "cycle")]
    while tables:
        deeper = []
        for prefix, table in tables:
            model = type(table)
            for key in model.model_fields:
                value = getattr(table, key)
                if isinstance(value, BaseModel):
                    deeper.append((f"{prefix}.{key}", value))
                    continue
                dim = field_dim(model, key)
                if dim is None or not dim.parameter:
                    continue
                if dim.loading is not None and cfg.cycle.loading != dim.loading:
                    continue
                if (dim.kinds is not None and cfg.geometry.kind not in dim.kinds) or (value is None and dim.when_given):
                    continue
                if dim.read is not None:  # the one SI form of a value said two ways (given either way)
                    value = getattr(table, dim.read)
                if isinstance(value, list):
                    for k, x in enumerate(value):
                        yield f"{prefix}.{key}.{k}", dim.dimension, x
                else:
                    yield f"{prefix}.{key}", dim.dimension, dim.unset if value is None else value
        tables = deeper


def mode_parameters() -> dict[str, tuple[str, float]]:
    """The parameters a loading mode alone has, from the schema: dotted path -> (the mode, its value when
    unset)."""
    out = {}
    for table, model in (("material", MaterialConfig), ("geometry", GeometryConfig), ("cycle", CycleConfig)):
        for key in model.model_fields:
            dim = field_dim(model, key)
            if dim is not None and dim.loading is not None:
                out[f"{table}.{key}"] = (dim.loading, dim.unset)
    return out


def _assign(data: dict, path: str, value) -> None:
    """Set a dotted path in a config table as written (lists extended by their index)."""
    parts = path.split(".")
    node = data
    for p in parts[:-1]:
        if isinstance(node, list):
            node = node[int(p)]
        else:
            if not isinstance(node.get(p), (dict, list)):
                node[p] = [node[p]] if p in node else {}  # a term parameter written as one value
            node = node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        if isinstance(node.get(last), list) and len(node[last]) == 1 and not last.isdigit():
            value = [value]  # a scalar parameter written as a one-element list stays one
        node[last] = value
    parent = data
    for p in parts[:-1]:
        parent = parent.get(p, {}) if isinstance(parent, dict) else {}
    for other in _EXCLUSIVE.get(path, ()):
        if isinstance(parent, dict):
            parent.pop(other, None)

