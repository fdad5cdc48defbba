"""The TOML that `deg` reads, from fitted values; and writing it into a config in place (tomlkit),
keeping the file's comments and its other sections."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import parameter_names

#: How a value of a dimension is written: (unit, scale from SI); dimensionless values as plain numbers.
WRITTEN_UNITS = {"pressure": ("kPa", 1e3), "voltage": ("kV", 1e3), "length": ("mm", 1e-3), "time": ("s", 1.0)}


def written_value(x: float, dimension: str, digits: int = 10):
    """A value as deg writes it into a config: a string with a readable unit, or a plain number, to
    ``digits`` significant digits (17: exactly the float)."""
    if dimension in WRITTEN_UNITS:
        unit, scale = WRITTEN_UNITS[dimension]
        return f"{x / scale:.{digits}g} {unit}"
    return float(f"{x:.{digits}g}")


def material_updates(model: str, parameters: dict) -> dict:
    """[material] keys for a fitted hyperelastic model (values as deg writes them, units from the registry)."""
    from ..core.materials import MODELS

    spec = MODELS[model]
    out = {"model": model}
    for name, v in parameters.items():
        dim = spec.parameter(name).dimension
        out[name] = [written_value(x, dim) for x in v] if isinstance(v, list) else written_value(v, dim)
    return out


def provenance_updates(fit) -> dict:
    """[material] keys that record what a fitted model was fitted on: its load cases and stretch range."""
    lo = min(c.stretch_range[0] for c in fit.per_case)
    hi = max(c.stretch_range[1] for c in fit.per_case)
    return {"fitted_load_cases": sorted({c.case for c in fit.per_case}),
            "fitted_stretch_range": [float(f"{lo:.6g}"), float(f"{hi:.6g}")]}


def viscoelastic_updates(fit, source: str) -> dict:
    """[material.viscoelastic] keys for fitted branches (moduli in kPa, times in s) and their source."""
    return {"shear_moduli": [written_value(g, "pressure") for g in fit.shear_moduli_Pa],
            "relaxation_times": [written_value(t, "time") for t in fit.relaxation_times_s],
            "source": source}


def breakdown_updates(coefficients_V_per_m, stretch_range) -> dict:
    return {"coefficients": [float(f"{c / 1e6:.10g}") for c in coefficients_V_per_m], "unit": "MV/m",
            "stretch_range": [float(f"{stretch_range[0]:.6g}"), float(f"{stretch_range[1]:.6g}")]}


def permittivity_updates(eps_F_per_m) -> dict:
    return {"permittivity": f"{eps_F_per_m:.6g} F/m"}


def covariance_updates(paths: list[str], covariance) -> dict:
    """[material.fit.NAME] keys: the fitted parameters' dotted paths and their covariance (what a
    ``distribution = "fit"`` uncertainty draws from), to 10 significant digits."""
    c = np.asarray(covariance, float)
    c = (c + c.T) / 2.0
    return {"parameters": list(paths), "covariance": [[float(f"{x:.10g}") for x in row] for row in c]}


def block_text(table: str, updates: dict) -> str:
    """A TOML table, ready to paste."""
    import tomlkit

    doc = tomlkit.document()
    node = doc
    parts = table.split(".")
    for p in parts[:-1]:
        node[p] = tomlkit.table(is_super_table=True)
        node = node[p]
    t = tomlkit.table()
    for k, v in updates.items():
        t[k] = v
    node[parts[-1]] = t
    return tomlkit.dumps(doc)


def write_into_config(path: Path, table: str, updates: dict, remove: tuple[str, ...] = (),
                      extra: tuple = ()) -> tuple[Path | None, bool]:
    """Put updates into ``[table]`` of the config at path, in place; keys in remove are deleted.

    A missing file is created from the bundled seed config (see ``config_write.write_config``).
    Returns (backup path or None, created).
    """
    from ..config_write import table_at, write_config

    def edit(doc):
        node = table_at(doc, table)
        for k in remove:
            if k in node and k not in updates:
                del node[k]
        for k, v in updates.items():
            node[k] = v
        import tomlkit

        for other, values in extra:  # whole tables of their own (a fit's covariance): replaced
            sub = table_at(doc, other)
            new = not len(sub)
            for k in [k for k in sub if k not in values]:
                del sub[k]
            for k, v in values.items():
                sub[k] = v
            if new:
                sub.add(tomlkit.nl())  # a blank line before the next table

    return write_config(path, edit)


def block_problem(table: str, updates: dict, remove: tuple[str, ...] = (), extra: tuple = ()) -> str | None:
    """Why deg would refuse the block (the fitted values as written, checked by the config's own schema, in the
    bundled seed config's [material]), or None: a fit never prints or writes what ``deg`` then rejects."""
    import copy

    from pydantic import ValidationError

    import numpy as np

    from ..config import MaterialConfig, breakdown_field_problem, describe_errors, read_config

    data = read_config(None)[0]
    material = copy.deepcopy(data["material"])
    parts = table.split(".")
    node = material
    for p in parts[1:]:
        node = node.setdefault(p, {})
    for k in remove:
        if k not in updates:
            node.pop(k, None)
    node.update(updates)
    for other, values in extra:
        sub = material
        for p in other.split(".")[1:]:
            sub = sub.setdefault(p, {})
        sub.clear()
        sub.update(values)
    try:
        checked = MaterialConfig.model_validate(material)
    except ValidationError as exc:
        return f"material.{describe_errors(exc)}"
    if table == "material.breakdown":  # a law deg accepts over the stretches it was fitted on
        lo, hi = checked.breakdown.stretch_range
        return breakdown_field_problem(checked.breakdown, np.linspace(lo, hi, 512), "inside the fitted range")
    return None


def hyperelastic_remove(model: str) -> tuple[str, ...]:
    """Keys of other models to delete when a fitted model is written."""
    from ..core.materials import MODELS

    return tuple(sorted(p for p in parameter_names() if p not in MODELS[model].names))
