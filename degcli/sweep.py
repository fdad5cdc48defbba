"""Design sweeps: which parameter, over what range, validated, and run on the batch engine.

A parameter is a numeric key of the config by its dotted path (``cycle.lambda_m``,
``geometry.L3``, ``material.mu.0``, ``material.breakdown.coefficients.3``) or a short alias.
Values are SI (breakdown coefficients in the config's breakdown unit).
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass

import numpy as np

from .config import ConfigError, DegConfig, design_values, parse_config
from .units import UnitError, parse_quantity

ALIASES = {
    "lambda_m": "cycle.lambda_m", "lambda_min": "cycle.lambda_min", "phi_in": "cycle.phi_in",
    "phi_out": "cycle.phi_out", "breakdown_safety": "cycle.breakdown_safety", "min_stress": "cycle.min_stress",
    "L1": "geometry.L1", "L2": "geometry.L2", "L3": "geometry.L3",
    "mu": "material.mu.0", "alpha": "material.alpha.0", "Jlim": "material.Jlim",
    "permittivity": "material.permittivity", "density": "material.density",
    "rupture_stretch": "material.rupture_stretch",
}

#: SI unit shown for a parameter path (by prefix).
_DIMENSIONS = (
    ("cycle.phi_", "voltage", "V"), ("cycle.min_stress", "pressure", "Pa"), ("geometry.", "length", "m"),
    ("material.mu.", "pressure", "Pa"), ("material.permittivity", "permittivity", "F/m"),
    ("material.density", "density", "kg/m^3"),
)


def dimension_of(path: str) -> tuple[str, str]:
    """(dimension name, SI unit) of a parameter path."""
    for prefix, dim, unit in _DIMENSIONS:
        if path.startswith(prefix):
            return dim, unit
    return "dimensionless", ""


def resolve_parameter(cfg: DegConfig, name: str) -> str:
    """The dotted path of a parameter name or alias; ConfigError naming the closest valid one."""
    valid = sorted(design_values(cfg))
    if name in ALIASES and ALIASES[name] in valid:
        return ALIASES[name]
    if name in valid:
        return name
    close = difflib.get_close_matches(name, list(ALIASES) + valid, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ConfigError(f"unknown parameter {name!r}{hint}; parameters: {', '.join(ALIASES)} or a dotted path "
                      "such as cycle.lambda_m, material.mu.0, material.breakdown.coefficients.3")


def parse_value(path: str, value, option: str) -> float:
    dim, _ = dimension_of(path)
    try:
        return parse_quantity(value, dim)
    except UnitError as exc:
        raise ConfigError(f"{option}: {exc} (for {path})") from None


def default_range(cfg: DegConfig, path: str) -> tuple[float, float]:
    """A sensible range for a parameter when none is given."""
    values = design_values(cfg)
    c = cfg.cycle
    if path == "cycle.lambda_m":
        hi = cfg.material.breakdown.stretch_range[1]
        if cfg.material.rupture_stretch is not None:
            hi = min(hi, cfg.material.rupture_stretch)
        if not math.isfinite(hi):
            hi = 2.0 * c.lambda_m
        if cfg.material.model == "gent":
            from .core.materials import gent_locking_stretch

            hi = min(hi, 0.98 * float(gent_locking_stretch(cfg.material.Jlim)))
        return c.lambda_min + 0.02 * (hi - c.lambda_min), hi
    if path == "cycle.lambda_min":
        return min(1.0, c.lambda_min), c.lambda_min + 0.5 * (c.lambda_m - c.lambda_min)
    if path == "cycle.phi_out":
        return 1.05 * c.phi_in, 20.0 * c.phi_in
    if path == "cycle.breakdown_safety":
        return 1.0, 3.0
    if path == "cycle.min_stress":
        return 0.0, 0.2 * float(np.max(values.get("material.mu.0", 1e4)))
    v = values[path]
    if not math.isfinite(v) or v == 0:
        raise ConfigError(f"{path} has no value in the config to centre a default range on: give --from and --to")
    return (0.5 * v, 2.0 * v) if v > 0 else (2.0 * v, 0.5 * v)


def _set_path(data: dict, path: str, value: float) -> None:
    parts = path.split(".")
    node = data
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    if path == "material.permittivity":
        data["material"]["relative_permittivity"] = None


def _with_values(cfg: DegConfig, assignment: dict[str, float]) -> dict:
    data = copy.deepcopy(cfg.model_dump())
    if not isinstance(data["material"]["mu"], list):
        data["material"]["mu"] = [data["material"]["mu"]]
    for path, v in assignment.items():
        _set_path(data, path, float(v))
    # unset optional values stay unset
    return {sec: {k: v for k, v in tbl.items() if v is not None} if isinstance(tbl, dict) else tbl
            for sec, tbl in data.items()}


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its path and values (SI)."""

    path: str
    values: np.ndarray
    log: bool = False

    @property
    def unit(self) -> str:
        return dimension_of(self.path)[1]


def make_axis(cfg: DegConfig, name: str, start=None, stop=None, steps: int = 100, log: bool = False,
              option_suffix: str = "") -> Axis:
    """One axis of a sweep; option_suffix names the command-line options in messages ("2": --from2)."""
    path = resolve_parameter(cfg, name)
    lo, hi = default_range(cfg, path)
    if start is not None:
        lo = parse_value(path, start, f"--from{option_suffix}")
    if stop is not None:
        hi = parse_value(path, stop, f"--to{option_suffix}")
    if steps < 2:
        raise ConfigError(f"--steps{option_suffix}: need at least 2 points per axis, got {steps}")
    if log:
        if lo <= 0 or hi <= 0:
            raise ConfigError(f"--log{option_suffix}: a logarithmic range needs positive ends, got {lo:g} to {hi:g} for {path}")
        values = np.geomspace(lo, hi, steps)
    else:
        values = np.linspace(lo, hi, steps)
    return Axis(path, values, log)


def check_axes(cfg: DegConfig, axes: list[Axis]) -> None:
    """Refuse a sweep whose range leaves the valid domain: validate the config at every corner."""
    corners = [[]]
    for ax in axes:
        corners = [c + [(ax.path, v)] for c in corners for v in (ax.values[0], ax.values[-1])]
    for corner in corners:
        assignment = dict(corner)
        where = ", ".join(f"{p} = {v:g}" for p, v in assignment.items())
        try:
            parse_config(_with_values(cfg, assignment), "sweep")
        except ConfigError as exc:
            msg = str(exc).removeprefix("sweep: ")
            raise ConfigError(f"the sweep range leaves the valid designs at {where}: {msg}") from None


#: Output columns: summary key -> name, like the JSON keys of ``deg cycle run``.
COLUMNS = {
    "energy_J.harvested": "harvested_J",
    "energy_density.J_per_g": "harvested_J_per_g",
    "energy_J.stretch_work": "stretch_work_J",
    "d_prime_event": "event",
    "states.d_prime.stretch": "d_prime_stretch",
    "states.d_prime.voltage_V": "d_prime_voltage_V",
    "states.c.charge_C": "charge_C",
    "states.c.breakdown_margin": "breakdown_margin",
    "states.c.tension_margin_Pa": "tension_margin_Pa",
    "infeasible": "infeasible",
    "within_limits": "within_limits",
    "balance_residual": "balance_residual",
}


def run_sweep(cfg: DegConfig, axes: list[Axis], progress=None) -> dict[str, np.ndarray]:
    """Every design of the grid (first axis slowest), flattened: the swept values and the summaries."""
    from .config import build_design
    from .core.batch import summarise_cycles

    check_axes(cfg, axes)
    grids = np.meshgrid(*[a.values for a in axes], indexing="ij")
    n = grids[0].size
    overrides = {a.path: g.ravel() for a, g in zip(axes, grids)}
    membrane, spec = build_design(cfg, n, overrides)
    out = summarise_cycles(membrane, spec, progress=progress)
    mass_g = membrane.mass_kg * 1e3
    out["harvested_J_per_g"] = out["harvested_J"] / mass_g
    return {**{a.path: overrides[a.path] for a in axes}, **out}


def best_index(points: dict[str, np.ndarray]) -> int | None:
    """The design that harvests most among those within limits (None when none is)."""
    ok = points["within_limits"] & np.isfinite(points["harvested_J"])
    if not ok.any():
        return None
    h = np.where(ok, points["harvested_J"], -np.inf)
    return int(np.argmax(h))


def columns(points: dict[str, np.ndarray], axes: list[Axis]) -> dict[str, np.ndarray]:
    """The sweep's output columns in order: the swept parameters, then :data:`COLUMNS`."""
    from .core.legs import event_names

    out = {a.path: points[a.path] for a in axes}
    for col, key in COLUMNS.items():
        v = points[key]
        out[col] = event_names(v) if key == "event" else v
    return out
