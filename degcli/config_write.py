"""Writing into a config file in place (tomlkit): comments and other sections kept, the result validated
before anything is written, the previous version backed up, the write atomic.

A read-only target is refused; a symlink is written through to its target.
"""

from __future__ import annotations

import os
import shutil
import tomllib
from importlib import resources
from pathlib import Path

from .config import BUNDLED_CONFIG, ConfigError, parse_config
from .files import write_text


def backup_path(path: Path) -> Path:
    """NAME.bak, or NAME.bak.N when that exists."""
    bak = path.with_name(path.name + ".bak")
    k = 1
    while bak.exists():
        bak = path.with_name(f"{path.name}.bak.{k}")
        k += 1
    return bak


def write_config(path: Path, edit, base_text: str | None = None) -> tuple[Path | None, bool]:
    """Apply ``edit(doc)`` (a tomlkit document) to the config at path and write it back.

    A missing file is created from base_text (default: the bundled seed config). An existing file must
    parse; it is backed up first (``NAME.bak``). The result must validate as a config; nothing is written
    otherwise. Returns (backup path or None, created).
    """
    import tomlkit

    path = Path(path)
    if path.is_symlink():
        path = path.resolve()
    created = not path.exists()
    if created:
        text = base_text if base_text is not None else (
            resources.files("degcli.data").joinpath(BUNDLED_CONFIG).read_text(encoding="utf-8"))
    else:
        if path.is_dir():
            raise ConfigError(f"{path}: is a folder; nothing written")
        if not os.access(path, os.W_OK):
            raise ConfigError(f"{path}: is read-only; nothing written")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{path}: cannot read ({type(exc).__name__}); nothing written") from None
        try:
            tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: invalid TOML ({exc}); nothing written") from None
    doc = tomlkit.parse(text)
    try:
        edit(doc)
    except (TypeError, ValueError, KeyError, IndexError, AttributeError) as exc:
        raise ConfigError(f"{path}: cannot put the values into this file ({exc}); nothing written") from None
    new_text = tomlkit.dumps(doc)
    parse_config(tomllib.loads(new_text), f"{path} (after the update; nothing written)")
    backup = None
    if not created:
        backup = backup_path(path)
        shutil.copy2(path, backup)
    write_text(path, new_text)
    return backup, created


def set_path(doc, path: str, value) -> None:
    """Set a dotted path (``cycle.phi_in``, ``material.mu.0``) in a tomlkit document: a list element by
    its index, a scalar term parameter as its only term."""
    import tomlkit

    parts = path.split(".")
    node = doc
    for p in parts[:-1]:
        if p.isdigit():
            node = node[int(p)]
            continue
        if p not in node:
            node[p] = tomlkit.table()
        nxt = node[p]
        if not isinstance(nxt, (dict, list)) and parts[-1] == "0" and p == parts[-2]:
            node[p] = value  # a term parameter written as one value
            return
        node = nxt
    last = parts[-1]
    if last.isdigit():
        node[int(last)] = value
    elif isinstance(node.get(last), list) and len(node[last]) == 1:
        node[last] = [value]
    else:
        node[last] = value
