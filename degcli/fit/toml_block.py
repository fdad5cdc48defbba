"""The TOML that `deg` reads, from fitted values; and writing it into a config in place (tomlkit),
keeping the file's comments and its other sections."""

from __future__ import annotations

import os
import shutil
import tempfile
import tomllib
from importlib import resources
from pathlib import Path

from ..config import BUNDLED_CONFIG, ConfigError, parameter_names, parse_config

#: How a value of a dimension is written: (unit, scale from SI); dimensionless values as plain numbers.
WRITTEN_UNITS = {"pressure": ("kPa", 1e3)}


def written_value(x: float, dimension: str):
    """A value as deg writes it into a config: a string with a readable unit, or a plain number."""
    if dimension in WRITTEN_UNITS:
        unit, scale = WRITTEN_UNITS[dimension]
        return f"{x / scale:.10g} {unit}"
    return float(f"{x:.10g}")


def material_updates(model: str, parameters: dict) -> dict:
    """[material] keys for a fitted hyperelastic model (values as deg writes them, units from the registry)."""
    from ..core.materials import MODELS

    spec = MODELS[model]
    out = {"model": model}
    for name, v in parameters.items():
        dim = spec.parameter(name).dimension
        out[name] = [written_value(x, dim) for x in v] if isinstance(v, list) else written_value(v, dim)
    return out


def breakdown_updates(coefficients_V_per_m, stretch_range) -> dict:
    return {"coefficients": [float(f"{c / 1e6:.10g}") for c in coefficients_V_per_m], "unit": "MV/m",
            "stretch_range": [float(f"{stretch_range[0]:.6g}"), float(f"{stretch_range[1]:.6g}")]}


def permittivity_updates(eps_F_per_m) -> dict:
    return {"permittivity": f"{eps_F_per_m:.6g} F/m"}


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


def _backup_path(path: Path) -> Path:
    bak = path.with_name(path.name + ".bak")
    k = 1
    while bak.exists():
        bak = path.with_name(f"{path.name}.bak.{k}")
        k += 1
    return bak


def write_into_config(path: Path, table: str, updates: dict, remove: tuple[str, ...] = ()) -> tuple[Path | None, bool]:
    """Put updates into ``[table]`` of the config at path, in place; keys in remove are deleted.

    A missing file is created from the bundled seed config. The file is backed up first
    (``NAME.bak``, or ``NAME.bak.N`` when that exists), the result must validate, and it is
    written atomically. Returns (backup path or None, created).
    """
    import tomlkit

    path = Path(path)
    created = not path.exists()
    if created:
        text = resources.files("degcli.data").joinpath(BUNDLED_CONFIG).read_text(encoding="utf-8")
    else:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{path}: cannot read ({type(exc).__name__}); nothing written") from None
        try:
            tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: invalid TOML ({exc}); nothing written") from None
    doc = tomlkit.parse(text)
    node = doc
    for p in table.split("."):
        if p not in node:
            node[p] = tomlkit.table()
        node = node[p]
    for k in remove:
        if k in node and k not in updates:
            del node[k]
    for k, v in updates.items():
        node[k] = v
    new_text = tomlkit.dumps(doc)
    parse_config(tomllib.loads(new_text), f"{path} (after the update; nothing written)")
    backup = None
    if not created:
        backup = _backup_path(path)
        shutil.copy2(path, backup)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(new_text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return backup, created


def hyperelastic_remove(model: str) -> tuple[str, ...]:
    """Keys of other models to delete when a fitted model is written."""
    from ..core.materials import MODELS

    return tuple(sorted(p for p in parameter_names() if p not in MODELS[model].names))
