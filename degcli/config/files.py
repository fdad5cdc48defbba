"""Reading a config file (TOML, UTF-8), or the bundled seed config, and validating it."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from ..errors import ConfigError
from ..files import read_user_text
from .schema import DegConfig
from .wording import parse_config

BUNDLED_CONFIG = "vhb4910.toml"


def read_config(path: str | Path | None = None) -> tuple[dict, str, str]:
    """Read a TOML config without validating it; no path: the bundled seed config.

    Returns (data, name, source): the table, the file's stem and how messages name the file.
    """
    if path is None:
        text = resources.files("degcli.data").joinpath(BUNDLED_CONFIG).read_text(encoding="utf-8")
        source, name = f"(bundled) {BUNDLED_CONFIG}", Path(BUNDLED_CONFIG).stem
    else:
        p = Path(path)
        source, name = str(p), p.stem
        text = read_user_text(p, "config file", "TOML")
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source}: invalid TOML: arrays or tables nested too deeply") from None
    return data, name, source


def load_config(path: str | Path | None = None) -> tuple[DegConfig, str]:
    """Read and validate a TOML config; no path: the bundled seed config. Returns (config, name)."""
    data, name, source = read_config(path)
    return parse_config(data, source), name
