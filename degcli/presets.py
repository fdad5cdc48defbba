"""Bundled material parameter sets: each a ``[material]`` table with its source and the date it was added.

In a config, ``[material] preset = "vhb4910"`` takes a set; any key given beside it overrides it.
"""

from __future__ import annotations

import difflib
import tomllib
from importlib import resources

from .errors import ConfigError

PACKAGE = "degcli.data.materials"


def preset_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files(PACKAGE).iterdir() if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    """The TOML text of a preset (its comments included)."""
    if name not in preset_names():
        close = difflib.get_close_matches(name, preset_names(), n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]}?)" if close else f" (bundled: {', '.join(preset_names())})"
        raise ConfigError(f"unknown material preset {name!r}{hint}")
    return resources.files(PACKAGE).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def preset_material(name: str) -> dict:
    """The [material] table of a preset."""
    return tomllib.loads(preset_text(name))["material"]


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


#: keys that give one quantity either way (a config gives exactly one of each pair)
_EITHER = (("permittivity", "relative_permittivity"),)


def apply_preset(data: dict, source: str) -> dict:
    """Replace ``material.preset`` by the preset's table, with the config's own keys over it."""
    material = data.get("material")
    if not isinstance(material, dict) or "preset" not in material:
        return data
    name = material["preset"]
    if not isinstance(name, str):
        raise ConfigError(f"{source}: material.preset: expected a preset name, got {name!r}")
    try:
        base = preset_material(name)
    except ConfigError as exc:
        raise ConfigError(f"{source}: material.preset: {exc}") from None
    own = {k: v for k, v in material.items() if k != "preset"}
    for pair in _EITHER:  # one quantity given the other way beside the preset replaces the preset's
        if any(k in own for k in pair):
            base = {k: v for k, v in base.items() if k not in pair}
    if "model" in own and own["model"] != base.get("model"):
        # another model: the preset's hyperelastic parameters do not apply
        from .core.materials import MODELS

        names = {p.name for m in MODELS.values() for p in m.parameters}
        base = {k: v for k, v in base.items() if k not in names}
    return {**data, "material": _merge(base, own)}
